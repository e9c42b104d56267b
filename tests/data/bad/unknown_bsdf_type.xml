<scene version="3.0.0">
    <shape type="rectangle">
        <bsdf type="difuse"/>
    </shape>
</scene>
