<scene version="3.0.0">
    <bsdf type="twosided" id="front">
        <ref id="back"/>
    </bsdf>
    <bsdf type="twosided" id="back">
        <ref id="front"/>
    </bsdf>
    <shape type="rectangle">
        <ref id="front"/>
    </shape>
</scene>
