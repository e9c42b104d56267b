<scene version="3.0.0">
    <bsdf type="diffuse" id="white"/>
    <shape type="rectangle">
        <ref id="whit"/>
    </shape>
</scene>
